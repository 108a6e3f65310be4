(* Mocks of the Tc2_MC2 / Tc2_System parts the generated MAIN and
   FB_CamSetup use, for the ST interpreter. They follow the documented
   PLCopen / Beckhoff semantics (Infosys pages "General rules for MC function
   blocks", MC_Power, MC_Reset, MC_SetPosition, MC_GearInMultiMaster,
   MC_GearOut, MC_ExtSetPointGenEnable / -Disable / -Feed, ST_AxisStatus,
   PlcTaskSystemInfo, GETCURTASKINDEXEX): an Execute block starts on a
   rising edge of Execute, is Busy while its NC command runs (GVL_MockNc.
   nCycles cycles), then Done or Error + ErrorID; the outputs stay while
   Execute stays TRUE and are reset when it is FALSE (shown for one cycle
   if the command ends with Execute already FALSE); an edge while Busy
   starts nothing. An Enable block (MC_Power, MC_GearInMultiMaster) acts
   while Enable is TRUE; MC_GearInMultiMaster couples on the rising edge and
   Enable FALSE ends the command without decoupling the slave. What a page
   leaves open is an assumption stated at the block. The mock ids
   (16#7xxx) are the mocks', not Beckhoff's. Every block counts on the
   axes what must never happen, so a test can fail on it. *)
TYPE ST_AxisStatus :
STRUCT
    NotMoving : BOOL;
    SynchronizedMotion : BOOL;  (* PLCopen state: coupled as a slave *)
    Coupled : BOOL;             (* NcToPlc.CoupleState: coupled as a slave *)
    Homed : BOOL;
    Error : BOOL;
    ErrorId : UDINT;
END_STRUCT
END_TYPE
TYPE NCTOPLC_AXIS_REF :
STRUCT
    SetPos : LREAL;
    ActPos : LREAL;
    SetVelo : LREAL;
END_STRUCT
END_TYPE
TYPE MC_CAM_REF :
STRUCT
    pArray : UDINT;
    ArraySize : UDINT;
    TableType : UDINT;
    NoOfRows : UDINT;
    NoOfColumns : UDINT;
END_STRUCT
END_TYPE
TYPE PlcTaskSystemInfo :
STRUCT
    CycleTime : UDINT;   (* set cycle time of the task, multiples of 100 ns *)
    CycleCount : UDINT;
END_STRUCT
END_TYPE

FUNCTION_BLOCK AXIS_REF
VAR
    NcToPlc : NCTOPLC_AXIS_REF;
    Status : ST_AxisStatus;        (* updated by ReadStatus only, as in Tc2_MC2 *)
    bMoving : BOOL;                (* test input: the axis moves by itself *)
    bHomed : BOOL;                 (* test input: homed *)
    bFault : BOOL;                 (* test input: an axis error, until MC_Reset *)
    nFaultId : UDINT;
    nFailResetId : UDINT;          (* test inputs: the command fails with this id *)
    nFailSetPosId : UDINT;
    nFailGearId : UDINT;
    nFailGearOutId : UDINT;
    nFailExtId : UDINT;
    nFailExtOffId : UDINT;
    bPowered : BOOL;               (* NC state *)
    bCoupled : BOOL;               (* NC: slave of a gear or cam coupling *)
    bExtEnabled : BOOL;
    bFedMoving : BOOL;             (* fed with a velocity <> 0 this cycle *)
    bFollowMoving : BOOL;          (* a gear slave whose master moves *)
    nResets : UDINT;
    nSetPositions : UDINT;
    nGearings : UDINT;
    nGearOuts : UDINT;
    nExtEnables : UDINT;
    nExtDisables : UDINT;
    nFeeds : UDINT;
    fGearBase : LREAL;             (* slave set position at coupling *)
    aMasterBase : ARRAY[1..4] OF LREAL;
    aRatio : ARRAY[1..4] OF LREAL;
    fCoupleMisalign_mm : LREAL;    (* slave - master 1 set position at coupling *)
    fFirstFeedJump_mm : LREAL;     (* first fed position - set position *)
    nPowerOffWhileCoupled : UDINT;
    nPowerOffWhileExt : UDINT;
    nCoupleWhileCoupled : UDINT;
    nCoupleWhileMoving : UDINT;
    nMovedDuringCoupling : UDINT;
    nGearOutWhileMoving : UDINT;
    nSetPosWhileMoving : UDINT;
    nFeedWhileDisabled : UDINT;
    nDisableWhileFollowed : UDINT;
    (* camming *)
    nCamTableId : UDINT;
    fSlaveOffset : LREAL;
    nStartMode : INT;
    nCouplings : UDINT;
    nCamInWhileCoupled : UDINT;
    nFailCamInId : UDINT;
    nCoupledAt : UDINT;
    nDecoupledAt : UDINT;
END_VAR
METHOD ReadStatus
Status.NotMoving := NOT bMoving AND NOT bFedMoving AND NOT bFollowMoving;
Status.SynchronizedMotion := bCoupled;
Status.Coupled := bCoupled;
Status.Homed := bHomed;
Status.Error := bFault;
Status.ErrorId := nFaultId;
END_METHOD
END_FUNCTION_BLOCK

(* MC_Power: Status TRUE nCycles after Enable rises (FALSE at once on an
   axis error), FALSE nCycles after it falls; Error and ErrorID show the
   axis error ("or axis already signaling an error", TF5500 page; the
   Tc2_MC2 page: Status / Busy / Active / Error / ErrorID). *)
FUNCTION_BLOCK MC_Power
VAR_IN_OUT
    Axis : AXIS_REF;
END_VAR
VAR_INPUT
    Enable : BOOL;
    Enable_Positive : BOOL;
    Enable_Negative : BOOL;
    Override : LREAL := 100.0;
END_VAR
VAR_OUTPUT
    Status : BOOL;
    Busy : BOOL;
    Active : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    nLeft : INT;
    bOld : BOOL;
END_VAR
IF Enable <> bOld THEN
    nLeft := GVL_MockNc.nCycles;
END_IF
bOld := Enable;
IF nLeft > 0 THEN
    nLeft := nLeft - 1;
    IF nLeft = 0 THEN
        IF NOT Enable AND Axis.bPowered THEN
            IF Axis.bCoupled THEN
                Axis.nPowerOffWhileCoupled := Axis.nPowerOffWhileCoupled + 1;
            END_IF
            IF Axis.bExtEnabled THEN
                Axis.nPowerOffWhileExt := Axis.nPowerOffWhileExt + 1;
            END_IF
        END_IF
        Axis.bPowered := Enable AND Enable_Positive AND Enable_Negative;
    END_IF
END_IF
Busy := Enable;
Active := Enable AND Axis.bPowered;
Status := Axis.bPowered AND NOT Axis.bFault;
Error := Axis.bFault;
IF Axis.bFault THEN
    ErrorID := Axis.nFaultId;
ELSE
    ErrorID := 0;
END_IF
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_Reset
VAR_IN_OUT
    Axis : AXIS_REF;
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
        bShow := TRUE;
        IF Axis.nFailResetId <> 0 THEN
            Error := TRUE;
            ErrorID := Axis.nFailResetId;
        ELSE
            Done := TRUE;
            Axis.bFault := FALSE;
            Axis.nFaultId := 0;
            Axis.nResets := Axis.nResets + 1;
        END_IF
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

(* MC_SetPosition, absolute (Mode FALSE): the actual position is set, the
   set position with it keeping the lag; a virtual axis has none, so both
   become Position. Options (ST_SetPositionOptions) is not modelled. *)
FUNCTION_BLOCK MC_SetPosition
VAR_IN_OUT
    Axis : AXIS_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
    Position : LREAL;
    Mode : BOOL;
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
    fPos : LREAL;
    bRel : BOOL;
END_VAR
IF Execute AND NOT bOld THEN
    IF Busy THEN
        nEdgesWhileBusy := nEdgesWhileBusy + 1;
    ELSE
        nStarts := nStarts + 1;
        Done := FALSE;
        Error := FALSE;
        ErrorID := 0;
        IF Axis.bMoving OR Axis.bFedMoving OR Axis.bFollowMoving THEN
            Axis.nSetPosWhileMoving := Axis.nSetPosWhileMoving + 1;
        END_IF
        IF Axis.nFailSetPosId <> 0 THEN
            Error := TRUE;
            ErrorID := Axis.nFailSetPosId;
        ELSE
            Busy := TRUE;
            nLeft := GVL_MockNc.nCycles;
            fPos := Position;
            bRel := Mode;
        END_IF
    END_IF
END_IF
IF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        Done := TRUE;
        bShow := TRUE;
        IF bRel THEN
            Axis.NcToPlc.SetPos := Axis.NcToPlc.SetPos + fPos;
        ELSE
            Axis.NcToPlc.SetPos := fPos;
        END_IF
        Axis.NcToPlc.ActPos := Axis.NcToPlc.SetPos;
        Axis.nSetPositions := Axis.nSetPositions + 1;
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

(* MC_GearInMultiMaster. The page declares Master1 .. Master4 as
   "Reference To AXIS_REF" inputs; the interpreter has no references, so
   the mock takes them as VAR_IN_OUT (same call syntax) and never writes
   them. Coupling on the rising edge of Enable, InGear nCycles later; from
   then on the slave set position is its position at coupling plus the sum
   of ratio x (master - master at coupling): the superposition of the
   masters' movements. Enable FALSE ends the command, the slave stays
   coupled (the page); it is decoupled by MC_GearOut only. *)
FUNCTION_BLOCK MC_GearInMultiMaster
VAR_IN_OUT
    Master1 : AXIS_REF;
    Master2 : AXIS_REF;
    Master3 : AXIS_REF;
    Master4 : AXIS_REF;
    Slave : AXIS_REF;
END_VAR
VAR_INPUT
    Enable : BOOL;
    GearRatio1 : LREAL;
    GearRatio2 : LREAL;
    GearRatio3 : LREAL;
    GearRatio4 : LREAL;
END_VAR
VAR_OUTPUT
    InGear : BOOL;
    Busy : BOOL;
    Active : BOOL;
    CommandAborted : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
END_VAR
VAR
    bOld : BOOL;
    nLeft : INT;
    nStarts : UDINT;
    nMine : UDINT;
    aAtStart : ARRAY[1..4] OF LREAL;
    bMastersMove : BOOL;
END_VAR
bMastersMove := Master1.bMoving OR Master1.bFedMoving OR Master2.bMoving OR Master2.bFedMoving
    OR Master3.bMoving OR Master3.bFedMoving OR Master4.bMoving OR Master4.bFedMoving;
IF Enable AND NOT bOld THEN
    nStarts := nStarts + 1;
    InGear := FALSE;
    CommandAborted := FALSE;
    Error := FALSE;
    ErrorID := 0;
    IF Slave.bCoupled THEN
        Slave.nCoupleWhileCoupled := Slave.nCoupleWhileCoupled + 1;
    END_IF
    IF bMastersMove OR Slave.bMoving THEN
        Slave.nCoupleWhileMoving := Slave.nCoupleWhileMoving + 1;
    END_IF
    IF Slave.nFailGearId <> 0 OR NOT Slave.bPowered THEN
        Error := TRUE;
        IF Slave.nFailGearId <> 0 THEN
            ErrorID := Slave.nFailGearId;
        ELSE
            ErrorID := 16#7101;
        END_IF
    ELSE
        Busy := TRUE;
        nLeft := GVL_MockNc.nCycles;
        aAtStart[1] := Master1.NcToPlc.SetPos;
        aAtStart[2] := Master2.NcToPlc.SetPos;
        aAtStart[3] := Master3.NcToPlc.SetPos;
        aAtStart[4] := Master4.NcToPlc.SetPos;
        Slave.fCoupleMisalign_mm := Slave.NcToPlc.SetPos - Master1.NcToPlc.SetPos;
    END_IF
END_IF
IF Busy THEN
    nLeft := nLeft - 1;
    IF nLeft <= 0 THEN
        Busy := FALSE;
        IF aAtStart[1] <> Master1.NcToPlc.SetPos OR aAtStart[2] <> Master2.NcToPlc.SetPos
            OR aAtStart[3] <> Master3.NcToPlc.SetPos OR aAtStart[4] <> Master4.NcToPlc.SetPos THEN
            Slave.nMovedDuringCoupling := Slave.nMovedDuringCoupling + 1;
        END_IF
        Active := TRUE;
        InGear := TRUE;
        Slave.bCoupled := TRUE;
        Slave.nGearings := Slave.nGearings + 1;
        nMine := Slave.nGearings;
        Slave.fGearBase := Slave.NcToPlc.SetPos;
        Slave.aMasterBase[1] := Master1.NcToPlc.SetPos;
        Slave.aMasterBase[2] := Master2.NcToPlc.SetPos;
        Slave.aMasterBase[3] := Master3.NcToPlc.SetPos;
        Slave.aMasterBase[4] := Master4.NcToPlc.SetPos;
        Slave.aRatio[1] := GearRatio1;
        Slave.aRatio[2] := GearRatio2;
        Slave.aRatio[3] := GearRatio3;
        Slave.aRatio[4] := GearRatio4;
    END_IF
END_IF
(* The NC moves a coupled slave (this block is called every cycle). *)
IF Slave.bCoupled AND Slave.nGearings = nMine AND nMine > 0 THEN
    Slave.NcToPlc.SetPos := Slave.fGearBase
        + Slave.aRatio[1] * (Master1.NcToPlc.SetPos - Slave.aMasterBase[1])
        + Slave.aRatio[2] * (Master2.NcToPlc.SetPos - Slave.aMasterBase[2])
        + Slave.aRatio[3] * (Master3.NcToPlc.SetPos - Slave.aMasterBase[3])
        + Slave.aRatio[4] * (Master4.NcToPlc.SetPos - Slave.aMasterBase[4]);
    Slave.NcToPlc.ActPos := Slave.NcToPlc.SetPos;
    Slave.bFollowMoving := bMastersMove;
ELSE
    Slave.bFollowMoving := FALSE;
END_IF
IF (Busy OR Active) AND NOT Slave.bCoupled AND NOT Busy THEN
    Active := FALSE;
END_IF
IF NOT Enable THEN
    InGear := FALSE;
    Busy := FALSE;
    Active := FALSE;
    CommandAborted := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
bOld := Enable;
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_GearOut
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
        IF Slave.bMoving OR Slave.bFollowMoving THEN
            Slave.nGearOutWhileMoving := Slave.nGearOutWhileMoving + 1;
        END_IF
        IF Slave.nFailGearOutId <> 0 THEN
            Error := TRUE;
            ErrorID := Slave.nFailGearOutId;
        ELSIF NOT Slave.bCoupled THEN
            Error := TRUE;
            ErrorID := 16#7102;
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
        Slave.bCoupled := FALSE;
        Slave.bFollowMoving := FALSE;
        Slave.nGearOuts := Slave.nGearOuts + 1;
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

(* MC_ExtSetPointGenEnable (Tc2_MC2): Execute, Position (target position
   monitoring only), PositionType; Done, Busy, Error, ErrorID, Enabled
   (the generator's state whatever the command). *)
FUNCTION_BLOCK MC_ExtSetPointGenEnable
VAR_IN_OUT
    Axis : AXIS_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
    Position : LREAL;
    PositionType : INT;
END_VAR
VAR_OUTPUT
    Done : BOOL;
    Busy : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
    Enabled : BOOL;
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
        IF Axis.nFailExtId <> 0 THEN
            Error := TRUE;
            ErrorID := Axis.nFailExtId;
        ELSIF NOT Axis.bPowered OR PositionType <> POSITIONTYPE_ABSOLUTE THEN
            Error := TRUE;
            ErrorID := 16#7103;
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
        IF NOT Axis.bExtEnabled THEN
            Axis.nFeeds := 0;
        END_IF
        Axis.bExtEnabled := TRUE;
        Axis.nExtEnables := Axis.nExtEnables + 1;
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    Done := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
Enabled := Axis.bExtEnabled;
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK

FUNCTION_BLOCK MC_ExtSetPointGenDisable
VAR_IN_OUT
    Axis : AXIS_REF;
END_VAR
VAR_INPUT
    Execute : BOOL;
END_VAR
VAR_OUTPUT
    Done : BOOL;
    Busy : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
    Enabled : BOOL;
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
        IF Axis.nFailExtOffId <> 0 THEN
            Error := TRUE;
            ErrorID := Axis.nFailExtOffId;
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
        Axis.bExtEnabled := FALSE;
        Axis.bFedMoving := FALSE;
        Axis.nExtDisables := Axis.nExtDisables + 1;
    END_IF
END_IF
IF NOT Execute AND NOT Busy AND NOT bShow THEN
    Done := FALSE;
    Error := FALSE;
    ErrorID := 0;
END_IF
Enabled := Axis.bExtEnabled;
bShow := FALSE;
bOld := Execute;
END_FUNCTION_BLOCK

(* MC_ExtSetPointGenFeed, a function: the values go into the axis interface
   at once; the NC takes them as the set position and velocity. The return
   type is not used by MAIN (assumed BOOL). *)
FUNCTION MC_ExtSetPointGenFeed : BOOL
VAR_IN_OUT
    Axis : AXIS_REF;
END_VAR
VAR_INPUT
    Position : LREAL;
    Velocity : LREAL;
    Acceleration : LREAL;
    Direction : DINT;
END_VAR
IF NOT Axis.bExtEnabled THEN
    Axis.nFeedWhileDisabled := Axis.nFeedWhileDisabled + 1;
ELSE
    IF Axis.nFeeds = 0 THEN
        Axis.fFirstFeedJump_mm := Position - Axis.NcToPlc.SetPos;
    END_IF
    Axis.nFeeds := Axis.nFeeds + 1;
    Axis.NcToPlc.SetPos := Position;
    Axis.NcToPlc.ActPos := Position;
    Axis.NcToPlc.SetVelo := Velocity;
    Axis.bFedMoving := Velocity <> 0.0;
END_IF
MC_ExtSetPointGenFeed := TRUE;
END_FUNCTION

FUNCTION GETCURTASKINDEXEX : DINT
GETCURTASKINDEXEX := GVL_MockNc.nTaskIndex;
END_FUNCTION
