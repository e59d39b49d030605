# One library target per module; app/ is the `reach` binary that wires them.
add_subdirectory(core)   # reach_core: DSP and decoders, Eigen only, no I/O
add_subdirectory(eeg)    # reach_eeg: recording readers (dataset layout, GDF/EDF/BDF, .mat)
add_subdirectory(eval)   # reach_eval: offline evaluation protocol
add_subdirectory(app)    # reach: command-line program
