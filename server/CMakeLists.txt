# One library target per module; app/ is the `reach` binary that wires them.
add_subdirectory(core)   # reach_core: DSP, decoders, velocity model; Eigen only, no I/O
add_subdirectory(eeg)    # reach_eeg: recording readers and EEG sources
add_subdirectory(eval)   # reach_eval: offline evaluation protocol
# Further modules (each a folder with its own CMakeLists.txt) join when they exist.
foreach(module calib task study net service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(app)    # reach: command-line program
