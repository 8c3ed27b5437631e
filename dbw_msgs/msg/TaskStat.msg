# TaskStat.msg: dbw_msgs::msg::dds_::TaskStat_ of src/operator/dbw_msgs.idl (see there for units and meaning).
string<=15 name
uint32 period_us
uint32 exec_p50_us
uint32 exec_p99_us
uint32 exec_max_us
uint32 resp_p50_us
uint32 resp_p99_us
uint32 resp_max_us
uint32 overruns
uint32 misses
uint64 releases
uint32 rel_p99_us
uint32 rel_max_us
