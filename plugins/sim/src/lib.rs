//! flowgrasp-sim: the simulated work cell.
