(* Status of FB_GantryComp, one BOOL per bit of nStatus. *)
TYPE ST_GantryCompStatus :
STRUCT
    bFault : BOOL;        (* bit 0: non-finite input or result this cycle, outputs held *)
    bClamped : BOOL;      (* bit 1: an offset was limited to fMaxOffset_um *)
    bSlewLimited : BOOL;  (* bit 2: an offset change was limited to fMaxStep_um *)
    bOutOfRange : BOOL;   (* bit 3: a master is outside its tables, end values held *)
    bFaultLatched : BOOL; (* bit 6: a fault happened since the last bAcknowledge *)
    bReverseX : BOOL;     (* bit 8: master X moves -, its direction-dependent tables use the - values *)
    bReverseY : BOOL;     (* bit 9 *)
    bReverseZ : BOOL;     (* bit 10 *)
    nWord : WORD;         (* the status word itself *)
END_STRUCT
END_TYPE

