"""STEP solids (B-rep): exact planes and cylinders on the 6-DOF spatial pipeline."""
