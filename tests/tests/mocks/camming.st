(* TF5050 page MC_CamTableSelect (Tc2_MC2_Camming for TwinCAT 3): inputs
   Execute, Periodic, CamTableID; in/out CamTable only (no Master, Slave,
   MasterAbsolute, SlaveAbsolute: those are the TwinCAT 2 page's). *)
FUNCTION_BLOCK MC_CamTableSelect
VAR_IN_OUT
    CamTable : MC_CAM_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
    Periodic : BOOL;
    CamTableID : UDINT;
END_VAR
VAR_OUTPUT
    Done : BOOL;
    Busy : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    bOld : BOOL;
    bShow : BOOL;
    nLeft : INT;
    nStarts : UDINT;
    nEdgesWhileBusy : UDINT;
    nNeed : UDINT;
END_VAR
IF Execute AND NOT bOld THEN
    IF Busy THEN
        nEdgesWhileBusy := nEdgesWhileBusy + 1;
    ELSE
        nStarts := nStarts + 1;
        Done := FALSE;
        Error := FALSE;
        ErrorID := 0;
        IF GVL_MockNc.aInUse[CamTableID] THEN
            GVL_MockNc.aSelectWhileCoupled[CamTableID] := GVL_MockNc.aSelectWhileCoupled[CamTableID] + 1;
        END_IF
        IF CamTable.TableType = MC_TABLETYPE_MOTIONFUNCTION THEN
            nNeed := CamTable.NoOfRows * SIZEOF(MC_MotionFunctionPoint);
        ELSE
            nNeed := CamTable.NoOfRows * CamTable.NoOfColumns * 8;
        END_IF
        IF CamTable.pArray = 0 OR CamTable.NoOfRows < 2 OR CamTable.ArraySize < nNeed THEN
            Error := TRUE;
            ErrorID := GVL_MockNc.nErrBadTable;
        ELSE
            Busy := TRUE;
            nLeft := GVL_MockNc.nCycles;
        END_IF
    END_IF
END_IF
IF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        Done := TRUE;
        bShow := TRUE;
        GVL_MockNc.aLoaded[CamTableID] := TRUE;
        GVL_MockNc.nEvent := GVL_MockNc.nEvent + 1;
        GVL_MockNc.aSelectedAt[CamTableID] := GVL_MockNc.nEvent;
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    Done := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_ReadCamTableSlaveDynamics
VAR_INPUT
    Execute : BOOL;
    CamTableID : UDINT;
    MasterPosition : LREAL;
END_VAR
VAR_OUTPUT
    Done : BOOL;
    Busy : BOOL;
    SlavePosition : LREAL;
    SlaveVelocity : LREAL;
    SlaveAcceleration : LREAL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    bOld : BOOL;
    bShow : BOOL;
    nLeft : INT;
    nStarts : UDINT;
    nEdgesWhileBusy : UDINT;
    fMaster : LREAL;
END_VAR
IF Execute AND NOT bOld THEN
    IF Busy THEN
        nEdgesWhileBusy := nEdgesWhileBusy + 1;
    ELSE
        nStarts := nStarts + 1;
        Done := FALSE;
        Error := FALSE;
        ErrorID := 0;
        IF NOT GVL_MockNc.aLoaded[CamTableID] THEN
            Error := TRUE;
            ErrorID := GVL_MockNc.nErrNoTable;
        ELSE
            Busy := TRUE;
            nLeft := GVL_MockNc.nCycles;
            fMaster := MasterPosition;
        END_IF
    END_IF
END_IF
IF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        Done := TRUE;
        bShow := TRUE;
        (* The mock's table: 0.001 * master + 0.01 * table id (mm). *)
        SlavePosition := 0.001 * fMaster + 0.01 * DINT_TO_LREAL(CamTableID);
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    Done := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_CamIn
VAR_IN_OUT
    Master : AXIS_REF;
    Slave : AXIS_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
    MasterOffset : LREAL;
    SlaveOffset : LREAL;
    MasterScaling : LREAL;
    SlaveScaling : LREAL;
    StartMode : INT;
    CamTableID : UDINT;
END_VAR
VAR_OUTPUT
    InSync : BOOL;
    Busy : BOOL;
    Active : BOOL;
    CommandAborted : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    bOld : BOOL;
    bShow : BOOL;
    nLeft : INT;
    nStarts : UDINT;
    nEdgesWhileBusy : UDINT;
    nMine : UDINT;
END_VAR
IF Execute AND NOT bOld THEN
    IF Busy THEN
        nEdgesWhileBusy := nEdgesWhileBusy + 1;
    ELSE
        nStarts := nStarts + 1;
        InSync := FALSE;
        CommandAborted := FALSE;
        Error := FALSE;
        ErrorID := 0;
        IF Slave.bCoupled THEN
            Slave.nCamInWhileCoupled := Slave.nCamInWhileCoupled + 1;
        END_IF
        IF NOT GVL_MockNc.aLoaded[CamTableID] THEN
            Error := TRUE;
            ErrorID := GVL_MockNc.nErrNoTable;
        ELSIF Slave.nFailCamInId <> 0 THEN
            Error := TRUE;
            ErrorID := Slave.nFailCamInId;
        ELSE
            Busy := TRUE;
            nLeft := GVL_MockNc.nCycles;
            Slave.nCouplings := Slave.nCouplings + 1;
            nMine := Slave.nCouplings;
            Slave.bCoupled := TRUE;
            Slave.nCamTableId := CamTableID;
            Slave.fSlaveOffset := SlaveOffset;
            Slave.nStartMode := StartMode;
            GVL_MockNc.aInUse[CamTableID] := TRUE;
            GVL_MockNc.nEvent := GVL_MockNc.nEvent + 1;
            Slave.nCoupledAt := GVL_MockNc.nEvent;
        END_IF
    END_IF
END_IF
(* A coupling ends with MC_CamOut or is taken over by a newer MC_CamIn. *)
IF (Busy OR Active) AND (NOT Slave.bCoupled OR Slave.nCouplings <> nMine) THEN
    IF Slave.nCouplings <> nMine THEN
        CommandAborted := TRUE;
        bShow := TRUE;
    END_IF
    Busy := FALSE;
    Active := FALSE;
ELSIF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        Active := TRUE;
        InSync := TRUE;
        bShow := TRUE;
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    InSync := FALSE;
    CommandAborted := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_CamOut
VAR_IN_OUT
    Slave : AXIS_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
END_VAR
VAR_OUTPUT
    Done : BOOL;
    Busy : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    bOld : BOOL;
    bShow : BOOL;
    nLeft : INT;
    nStarts : UDINT;
    nEdgesWhileBusy : UDINT;
END_VAR
IF Execute AND NOT bOld THEN
    IF Busy THEN
        nEdgesWhileBusy := nEdgesWhileBusy + 1;
    ELSE
        nStarts := nStarts + 1;
        Done := FALSE;
        Error := FALSE;
        ErrorID := 0;
        Busy := TRUE;
        nLeft := GVL_MockNc.nCycles;
    END_IF
END_IF
IF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        Done := TRUE;
        bShow := TRUE;
        Slave.bCoupled := FALSE;
        GVL_MockNc.aInUse[Slave.nCamTableId] := FALSE;
        GVL_MockNc.nEvent := GVL_MockNc.nEvent + 1;
        Slave.nDecoupledAt := GVL_MockNc.nEvent;
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    Done := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK
