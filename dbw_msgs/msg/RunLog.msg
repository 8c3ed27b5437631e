# RunLog.msg: dbw_msgs::msg::dds_::RunLog_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint32 RUNLOG_CHUNK_MAX = 256

uint64 run_id
uint32 chunk_index
uint32 chunk_count
uint32 total_samples
RunSample[<=256] samples
