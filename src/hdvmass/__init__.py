"""hdvmass: mass estimation for heavy-duty vehicles from CAN signals."""
