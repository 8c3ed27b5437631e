# TaskStats.msg: dbw_msgs::msg::dds_::TaskStats_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint32 TASKS_MAX = 16

int64 stamp_ns
TaskStat[<=16] tasks
