(* gantrycomp paper-machine: MC_TableBasedPositionCompensation tables, one per drive, filled by
   F_GantryNcCompFill. Position: set position (mm); Compensation: the error (mm), see
   README.md. *)
VAR_GLOBAL CONSTANT
    nPointsX1 : UDINT := 1000;   (* drive X1: EXX1 *)
    nLastX1 : UDINT := 999;
    nPointsX2 : UDINT := 1000;   (* drive X2: EXX2 *)
    nLastX2 : UDINT := 999;
    nPointsY : UDINT := 1000;   (* drive Y: EYY *)
    nLastY : UDINT := 999;
END_VAR
VAR_GLOBAL
    aX1 : ARRAY[0..nLastX1] OF ST_PositionCompensationTableElement;
    stX1Param : ST_PositionCompensationTableParameter := (MinPosition := 0.0, MaxPosition := 2000.0, NoOfTableElements := nPointsX1, Direction := E_WorkDirection.WorkDirectionBoth, Modulo := FALSE);
    aX2 : ARRAY[0..nLastX2] OF ST_PositionCompensationTableElement;
    stX2Param : ST_PositionCompensationTableParameter := (MinPosition := 0.0, MaxPosition := 2000.0, NoOfTableElements := nPointsX2, Direction := E_WorkDirection.WorkDirectionBoth, Modulo := FALSE);
    aY : ARRAY[0..nLastY] OF ST_PositionCompensationTableElement;
    stYParam : ST_PositionCompensationTableParameter := (MinPosition := 0.0, MaxPosition := 1000.0, NoOfTableElements := nPointsY, Direction := E_WorkDirection.WorkDirectionBoth, Modulo := FALSE);
END_VAR
