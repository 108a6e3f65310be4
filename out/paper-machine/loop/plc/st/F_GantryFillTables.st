(* Fills every compensation table of paper-machine once; FB_GantryComp calls it on its first cycle. *)
FUNCTION F_GantryFillTables : BOOL

F_GantryFillEXX1_INV();
F_GantryFillEXX2_INV();
F_GantryFillEXY();
F_GantryFillEXZ();
F_GantryFillEYX();
F_GantryFillEYY_INV();
F_GantryFillEYZ();
F_GantryFillEZX();
F_GantryFillEZY();
GVL_GantryTables_bReady := TRUE;
F_GantryFillTables := TRUE;
END_FUNCTION

