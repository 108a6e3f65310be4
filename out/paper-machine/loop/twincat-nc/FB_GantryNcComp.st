(* gantrycomp: the table-based position compensation of every drive; the tables
   are filled on the first call; bError and nErrorId report the first failing axis. *)
FUNCTION_BLOCK FB_GantryNcComp
VAR_INPUT
    bEnable : BOOL;
END_VAR
VAR_OUTPUT
    bError : BOOL;
    nErrorId : UDINT;
END_VAR
VAR_IN_OUT
    stAxisX1 : AXIS_REF;
    stAxisX2 : AXIS_REF;
    stAxisY : AXIS_REF;
END_VAR
VAR
    bFilled : BOOL;
    fbCompX1 : MC_TableBasedPositionCompensation;
    fbCompX2 : MC_TableBasedPositionCompensation;
    fbCompY : MC_TableBasedPositionCompensation;
END_VAR

IF NOT bFilled THEN
    bFilled := F_GantryNcCompFill();
END_IF
bError := FALSE;
nErrorId := 0;
fbCompX1(Enable := bEnable, pTable := ADR(GVL_GantryNcComp.aX1), TableSize := SIZEOF(GVL_GantryNcComp.aX1), TableParameter := GVL_GantryNcComp.stX1Param, Ramp := 1.0, DisableMode := E_DisableMode.DisableModeHold, Axis := stAxisX1);
IF fbCompX1.Error AND NOT bError THEN
    bError := TRUE;
    nErrorId := fbCompX1.ErrorID;
END_IF
fbCompX2(Enable := bEnable, pTable := ADR(GVL_GantryNcComp.aX2), TableSize := SIZEOF(GVL_GantryNcComp.aX2), TableParameter := GVL_GantryNcComp.stX2Param, Ramp := 1.0, DisableMode := E_DisableMode.DisableModeHold, Axis := stAxisX2);
IF fbCompX2.Error AND NOT bError THEN
    bError := TRUE;
    nErrorId := fbCompX2.ErrorID;
END_IF
fbCompY(Enable := bEnable, pTable := ADR(GVL_GantryNcComp.aY), TableSize := SIZEOF(GVL_GantryNcComp.aY), TableParameter := GVL_GantryNcComp.stYParam, Ramp := 1.0, DisableMode := E_DisableMode.DisableModeHold, Axis := stAxisY);
IF fbCompY.Error AND NOT bError THEN
    bError := TRUE;
    nErrorId := fbCompY.ErrorID;
END_IF
END_FUNCTION_BLOCK
