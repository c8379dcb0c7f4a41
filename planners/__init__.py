"""planners: kinodynamic RRT, IRRT, velocity tuning (VT) and DSBP."""
