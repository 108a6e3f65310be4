(* The NC side shared by the mocks: the cam tables loaded and in use, an
   event clock, the task. *)
{attribute 'qualified_only'}
VAR_GLOBAL
    nCycles : INT := 3;               (* cycles an NC command takes *)
    aLoaded : ARRAY[0..63] OF BOOL;   (* cam table loaded into the NC *)
    aInUse : ARRAY[0..63] OF BOOL;    (* cam table of a coupled slave *)
    aSelectWhileCoupled : ARRAY[0..63] OF UDINT;
    aSelectedAt : ARRAY[0..63] OF UDINT;
    nEvent : UDINT;
    nTaskIndex : DINT := 1;
    nErrNoTable : UDINT := 16#7001;   (* the mock's ids, not Beckhoff's *)
    nErrBadTable : UDINT := 16#7002;
END_VAR
