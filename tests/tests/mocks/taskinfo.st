(* TwinCAT's system list: the task information, indexed by the task index
   GETCURTASKINDEXEX returns (page PlcTaskSystemInfo). *)
VAR_GLOBAL
    _TaskInfo : ARRAY[1..4] OF PlcTaskSystemInfo;
END_VAR
