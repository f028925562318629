"""What every layer uses: the Dr.Jit array types (backend), a working libLLVM (llvm),
float32 or float64 for a whole process (precision), random streams (rng), progress."""
